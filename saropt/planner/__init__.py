"""Local path planning: candidate paths in the perception field and their grade (eq. 5-7)."""
