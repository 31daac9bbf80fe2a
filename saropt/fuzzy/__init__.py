"""Local Mamdani fuzzy controller: the 27 rules of Table 2 and the priority map.

- :mod:`saropt.fuzzy.rules`: Table 2 as data;
- :mod:`saropt.fuzzy.membership`: the trapezoidal membership functions (``FuzzyConfig``);
- :mod:`saropt.fuzzy.reference`: the scikit-fuzzy control system (ground truth, slow;
  not imported here, since importing scikit-fuzzy takes most of a second);
- :mod:`saropt.fuzzy.fast`: the vectorised hot path, equal to the reference to rounding.
"""

from saropt.fuzzy.fast import priority, priority_map
from saropt.fuzzy.membership import UNIVERSES, FuzzyConfig, default_config
from saropt.fuzzy.rules import RULES, TERMS, rule_table

__all__ = [
    "RULES",
    "TERMS",
    "UNIVERSES",
    "FuzzyConfig",
    "default_config",
    "priority",
    "priority_map",
    "rule_table",
]
