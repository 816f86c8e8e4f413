"""Command-line interface: ``marsbullet <command>``."""
