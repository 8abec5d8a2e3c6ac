"""Controllers of the robots: gaits, whole-body control of Solo12."""
