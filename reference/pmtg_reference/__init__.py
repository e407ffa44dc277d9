"""The cross-simulator suite: this project's Minitaur against the reference,
pybullet 3.2.7's MinitaurGymEnv (see reference/README.md)."""
