"""Imports pybullet with its build-time banner silenced: pybullet's C code writes it to the
standard error on first import, among a command's own messages. Import this module before
anything that imports pybullet (``from lander_bringup import quiet_pybullet``)."""

from lander_bringup.cli import silenced_fd

with silenced_fd(2):
    import pybullet  # noqa: F401
