"""Jobs built from the layers that the CLI runs: the demo, perception training, the demo's report."""
