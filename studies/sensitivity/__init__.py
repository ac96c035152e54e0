"""Sensitivity studies: how the influence radius and the solver choice move accuracy and cost."""
