"""Sweeps: grid -> work units -> executor -> methods -> store."""
