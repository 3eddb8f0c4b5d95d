"""``python -m varact.bench``: the same as ``varact bench``."""

import sys

from varact.bench import main

sys.exit(main())
