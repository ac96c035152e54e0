"""``python -m studies``: see :mod:`studies.harness.cli`."""
from .harness.cli import main

main()
