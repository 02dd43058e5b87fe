"""Checks on a scene and a solve: the model's scope, the quality gate and the size guard."""
