"""What is simulated, as plain data: scenarios and presets, and each part of the true plant.

Each module holds a concept's validated, frozen data (the robot, its uncertainty, trajectories,
disturbances, the actuator, the sensors, the floor's traction); the compiled code of the same
concept is the module of the same name in :mod:`mecanum_gym.physics`. :mod:`~mecanum_gym.scenario.plant`
encodes an episode's true plant into the kernel's plant row.
"""
