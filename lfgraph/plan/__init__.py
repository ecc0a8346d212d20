"""The plan layer: a pipeline and its catalog compiled into (capture × node) tasks — the groups,
the code digests and fingerprints that key every node's store. Nothing here runs a stage."""
