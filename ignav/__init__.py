"""ignav: Transformer policies for image-goal navigation, trained by goal-conditioned behaviour cloning."""

from pathlib import Path

__version__ = "0.1.0"

# The Hydra configs every app composes: in a source checkout `ignav/conf` links to the repository's
# `conf/` (the one copy), and a built wheel ships them as package data in the same place.
CONF_DIR = Path(__file__).resolve().parent / "conf"
