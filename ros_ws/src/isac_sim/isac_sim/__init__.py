"""The world of the ISAC scenario: Bob, Eve, UAV kinematics, echoes, feedback, batch runs and figures."""
