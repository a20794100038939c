"""The `plant` process: the lockstep shell (`cli`), its I/O-free step (`lockstep`), its recording (`record`) and
its trajectory file (`trajectory`)."""
