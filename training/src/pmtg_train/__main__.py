"""`python -m pmtg_train`: the PPO experiments' command line."""
from __future__ import annotations

import sys

from .ppo import main

sys.exit(main())
