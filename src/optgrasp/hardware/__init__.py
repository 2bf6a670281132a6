"""Dynamixel Protocol 1.0 hardware layer: packets, bus, servo tables, arm driver, simulator."""
