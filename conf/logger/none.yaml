# No logger (tests); checkpoints and the offline report are still written to the run directory.
{}
