"""Deterministic rate methods: Kramers' formulas and the exact first-passage quadrature."""
