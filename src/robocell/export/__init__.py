"""robocell.export"""
