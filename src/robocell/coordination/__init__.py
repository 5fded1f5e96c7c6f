"""robocell.coordination"""
