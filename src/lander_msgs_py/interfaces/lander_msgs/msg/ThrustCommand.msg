# Thrusts requested by the controller, published on /lander/thrust_cmd.
# header.stamp: the controller's clock (simulation time under use_sim_time); frame_id "body".
# Force of thruster i on the vehicle: upper_n[i] * zeta_i and lower_n[i] * xi_i (body frame).

std_msgs/Header header
uint32 episode          # episode the command belongs to
uint64 tick             # controller tick counter (paper e.2, ctrlCnt)
uint64 state_tick       # simulator tick of the state this command was computed from
float64[4] upper_n      # requested upper thrusts (along zeta_i), N, before the plant's clipping
float64[4] lower_n      # requested lower thrusts (along xi_i), N, before the plant's clipping
float64 residual_q_n    # allocation residual |Q| of paper eq. 31 after clipping, N
float64 t_ref_s         # time on the guidance path of the reference used, s
float64[4] attitude_ref # attitude reference q_ref the command was computed for (x, y, z, w;
                        # world <- body): (0, 0, 0, 1) upright for the paper's GNC
bool thrust_off         # true when the controller has no path or no fresh state (all thrusts 0)
uint8 guidance_status   # GuidancePath.STATUS_* of the plan this command follows, or of the refused plan request
string guidance_message # the guidance's reason when that status is not optimal ("" otherwise)
uint32 path_id          # GuidancePath.path_id of the path followed (0: none)
