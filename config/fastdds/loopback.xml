<?xml version="1.0" encoding="UTF-8"?>
<!--
  The transport of every participant the project starts, unless a run opens the network:
  shared memory, and UDPv4 on the loopback interface only, for discovery and for what shared
  memory does not carry. Set through FASTRTPS_DEFAULT_PROFILES_FILE / FASTDDS_DEFAULT_PROFILES_FILE
  together with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, so that rmw_fastrtps leaves the
  transport to this file (with LOCALHOST it adds a locator of its own that opens sockets on
  every interface); see lander_msgs_py.rosenv.

  - useBuiltinTransports false: Fast DDS's default UDPv4 transport (every interface, multicast
    discovery) is not created; only the two below are.
  - interfaceWhiteList 127.0.0.1: the UDPv4 transport binds and sends on loopback only.
  - metatrafficUnicastLocatorList 127.0.0.1: discovery listens on loopback; with a unicast
    locator given, no multicast discovery locator is created.
  - initialPeersList 127.0.0.1: discovery is sent to the participants of this domain on this
    machine; maxInitialPeersRange 32: to the first 32 participant ports (the default, 4, leaves
    the fifth and later participants of a graph unable to find each other).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>lander_loopback_udp</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>lander_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="lander_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>lander_shm</transport_id>
          <transport_id>lander_loopback_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
