"""Hydra search-path plugin that adds each installed contactplan plugin's ``conf/`` folder."""
