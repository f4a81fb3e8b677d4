"""The compiled physics: where every number lives in the kernel's arrays, and the code that moves them.

A concept's data lives in :mod:`mecanum_gym.scenario` and its compiled code here, under the same
module name (``scenario/actuator.py`` and ``physics/actuator.py``, ``scenario/traction.py`` and
``physics/traction.py``...). :mod:`~mecanum_gym.physics.layout` names every index,
:mod:`~mecanum_gym.physics.dynamics` is the one derivative function, :mod:`~mecanum_gym.physics.integrator`
its solver and :mod:`~mecanum_gym.physics.kernel` the step of a batch. Nothing here imports the
rest of the package.
"""
