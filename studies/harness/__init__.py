"""The machinery of the studies: cases and their cache, executors, reports, regression, CLI."""
