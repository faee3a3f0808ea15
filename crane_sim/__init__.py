"""Simulated bridge crane: dynamics, camera, payload tracker and experiment."""
