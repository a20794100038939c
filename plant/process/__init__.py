"""The `plant` process: the lockstep shell (`cli`); its I/O-free step, trajectory file and recording: `plant.sim`."""
