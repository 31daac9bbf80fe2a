"""Branch-and-price for groups of three or more robots: pricing on the dual-adjusted map,
column generation with exact Lagrangian bounds, reduced-cost enumeration and a master
program over the columns left, large-neighbourhood search for the incumbent."""
