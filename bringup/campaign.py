#!/usr/bin/env python3
"""Campaigns (the paper's Table 2, the release envelope), on this machine or a Ray cluster:
``python bringup/campaign.py --help``."""

import sys

from lander_bringup.campaign import main

if __name__ == "__main__":
    sys.exit(main())
