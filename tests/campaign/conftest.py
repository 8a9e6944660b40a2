"""Ray, when a test starts it, runs as a local instance on the loopback interface only (see
wheelleg.campaign.runner.RAY_LOCAL_ONLY_ENV): set before any test imports ray."""

import os

from wheelleg.campaign.runner import RAY_LOCAL_ONLY_ENV

os.environ.setdefault(*RAY_LOCAL_ONLY_ENV)
