"""Dynamic checks of a stepping-stone contact plan, one registered checker per module."""
