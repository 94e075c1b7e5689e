"""Verification of the closed loop: Lyapunov certificates, ultimate bounds, the paper's
bound and their independent re-checks (cvxpy with Clarabel; SCS as a fallback)."""
