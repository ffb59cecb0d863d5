"""Perception: detections, the Detector protocol, the simulated detector, depth projection."""
