"""Python tools of the sensorless contact estimator.

Modules:
    scenario: scenario YAML files and the reference trajectories.
    plant, plant_force, plant_mesh: the simulated robot (Pinocchio).
    sim: the plant simulator, library and the contact-sim command.
    lcmlog: the generated LCM types, log writing and reading.
"""

__version__ = "0.1.0"
