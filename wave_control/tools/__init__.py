"""Command-line tools behind ``python -m wave_control <command>``."""
