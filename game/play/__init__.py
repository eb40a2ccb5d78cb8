"""``mgplay``: the game application and its command line.
"""
