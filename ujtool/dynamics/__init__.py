"""The designed robot's dynamics in MuJoCo: its bodies from the parts, the MJCF and URDF
exports, the tube and the simulated gait (`ujtool export`, `ujtool locomote`)."""
