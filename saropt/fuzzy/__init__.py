"""Local Mamdani fuzzy controller: the 27 rules of Table 2 and the priority map."""
