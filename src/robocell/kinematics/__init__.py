"""robocell.kinematics"""
