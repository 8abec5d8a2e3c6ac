"""The Hydra configs of contactplan (the repository's conf/ folder, installed as this package)."""
