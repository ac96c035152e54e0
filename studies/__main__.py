"""``python -m studies``: see :mod:`studies.harness.cli`."""
from .harness.cli import main

if __name__ == "__main__":  # worker processes (spawn) import this module as __mp_main__
    main()
