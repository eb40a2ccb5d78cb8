"""Foundations both sides share: conventions, quaternion and planar maths, springs, the
skeleton and motion arrays, forward kinematics, resampling, foot contacts, errors, atomic
writes, and the graph file format.
"""
