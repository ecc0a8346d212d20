"""The bottom layer: what every other layer may use and that imports no other lfgraph layer
(error vocabulary, fingerprints, locks, progress)."""
