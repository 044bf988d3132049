"""Python tools of the sensorless contact estimator.

Modules:
    scenario: scenario YAML files and the reference trajectories.
    robot: the robot as the tools see it: URDF links and their surface
        meshes (Pinocchio, with the C++ loader's rules).
    plant, plant_force, plant_mesh: the simulated robot (Pinocchio).
    sim: the plant simulator, library and the contact-sim command.
    contract: channel names, default LCM URL, the generated LCM types and
        their encoders (joint_state_v2_t with its HMAC), key files.
    logdata: the one checked LCM log reader and writer, logs as arrays.
    record, plot, evaluate, live, demo: the commands.
"""

__version__ = "0.1.0"
