"""pTLTL: syntax trees, text syntax, simplification, the vectorised robustness function, the
automaton, and a formula's thresholds per feature."""

from .robustness import (PreparedStates, prefix_robustness, prepare_states, robustness,
                         robustness_trace, satisfied, subformula_traces)
from .simplify import canonical, simplify
from .syntax import (FALSE, TRUE, Always, And, Atom, Bottom, Eventually, Formula, Next, Not, Or,
                     Release, Top, Until)
from .text import ParseError, parse, pretty, to_latex, to_stl, to_text
from .automaton import DFA, to_dfa
from .thresholds import atom_thresholds, threshold

__all__ = [
    "Formula", "Top", "Bottom", "TRUE", "FALSE", "Atom", "Not", "And", "Or", "Next",
    "Eventually", "Always", "Until", "Release",
    "parse", "ParseError", "to_text", "pretty", "to_latex", "to_stl",
    "simplify", "canonical",
    "robustness", "robustness_trace", "satisfied", "subformula_traces", "prefix_robustness",
    "prepare_states",
    "PreparedStates",
    "DFA", "to_dfa",
    "atom_thresholds", "threshold",
]
