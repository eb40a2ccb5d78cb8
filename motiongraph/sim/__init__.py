"""Simulation around the controller: input scripts, the fixed-step loop of headless runs,
path following, and the quality metrics that judge the motion.
"""
