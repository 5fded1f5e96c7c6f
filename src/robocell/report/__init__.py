"""robocell.report"""
