"""Parameters: the nodes' schemas (one YAML each), scenario files, the one builder."""
