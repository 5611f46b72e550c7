"""Thin rclpy nodes: parameters in, messages in, one call into ``wave_control.core``, out."""
