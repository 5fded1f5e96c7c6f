"""robocell.geometry"""
