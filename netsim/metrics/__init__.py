"""Observers: metrics computed from the world and the robots' maps, apart from robot code."""
