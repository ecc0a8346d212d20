"""The seed paper's focal-stack α grid: the default of ``focal-stack`` and ``alpha-search``."""

#: α = −2 : 0.21 : 2 (MATLAB colon semantics: 20 values), as the seed paper's focal stack.
PAPER_ALPHA = {"start": -2.0, "stop": 2.0, "step": 0.21}
