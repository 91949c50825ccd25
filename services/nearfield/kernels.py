"""The state layout under its former name, for importers not yet moved to :mod:`.layout`."""
from .layout import *  # noqa: F401,F403
