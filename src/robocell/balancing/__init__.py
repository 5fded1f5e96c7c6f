"""robocell.balancing"""
