"""robocell.motion"""
