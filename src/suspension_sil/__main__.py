"""`python -m suspension_sil` is the `suspension-sil` command."""

import sys

from .cli import main

sys.exit(main())
