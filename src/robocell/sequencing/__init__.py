"""robocell.sequencing"""
