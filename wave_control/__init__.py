"""wave_control: sensorless wave-based control of a motor-driven flexible chain."""

__version__ = '0.1.0'
