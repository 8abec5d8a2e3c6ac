"""Example contactplan plugin; importing it registers the ``random_shooting`` searcher."""

from contactplan_example.random_shooting import RandomShooting

__all__ = ["RandomShooting"]
