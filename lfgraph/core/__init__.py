"""The bottom layer, importing no other lfgraph layer: the error vocabulary, fingerprints,
file locks, progress reporting and the deprecation aliases of moved modules."""
