"""Reference engines for cross-checks and speed comparisons (optional extras)."""
