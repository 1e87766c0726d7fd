"""``python -m motionconv``: the command line."""

import sys

from motionconv.commands.main import main

sys.exit(main())
