"""ignav: Transformer policies for image-goal navigation, trained by goal-conditioned behaviour cloning."""

__version__ = "0.1.0"
