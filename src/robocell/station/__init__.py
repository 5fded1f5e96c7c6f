"""robocell.station"""
