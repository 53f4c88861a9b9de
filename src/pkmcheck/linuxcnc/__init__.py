"""The LinuxCNC side of a machine (docs/linuxcnc.md): :mod:`.config` writes its LinuxCNC
2.9 configuration, :mod:`.kins` the C source of its kinematics module, :mod:`.varfile`
reads LinuxCNC's parameter file for the program filter.

Imported by ``pkmcheck linuxcnc`` and ``pkmcheck filter`` only: the core never loads it.
"""
