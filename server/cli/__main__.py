"""`python -m server.cli` is `walker`."""

import sys

from .main import main

sys.exit(main())
