"""robocell.sync"""
