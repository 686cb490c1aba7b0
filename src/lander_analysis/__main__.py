"""``python -m lander_analysis report RUN.mcap [--out DIR] [--json]`` and
``python -m lander_analysis recover RUN.mcap [-o OUT]``: see report.py and recover.py."""

import sys

from lander_analysis.report import main

sys.exit(main())
