"""robocell.viewer"""
