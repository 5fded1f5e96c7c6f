"""robocell.robots"""
