"""``mgview``: the clip and graph viewer and its time slider.
"""
