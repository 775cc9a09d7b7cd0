"""Allow ``python -m quadcrawl``."""

import sys

from quadcrawl.cli import main

sys.exit(main())
