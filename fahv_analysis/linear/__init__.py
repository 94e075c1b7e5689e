"""Linear analysis of the closed loop: operating points, exact linearization, loop breaks
and stability margins (SPEC 7.2, 7.3)."""
