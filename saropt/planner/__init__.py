"""Local path planning: candidate paths in the perception field and their grade (eq. 8-10)."""
