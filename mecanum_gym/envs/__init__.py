"""The Gymnasium envs: ``MecanumTrack-v0``, its native vector twin, and what they share.

Both envs are a batch of the one simulator (:mod:`~mecanum_gym.envs.simulator`); the observation,
``info`` and the arguments are defined once for both.
"""
