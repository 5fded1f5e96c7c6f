"""robocell.taskplan"""
