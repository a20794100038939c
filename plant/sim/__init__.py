"""The plant's simulation library, without I/O: its lockstep step (`lockstep.PlantCore`), its trajectory file
(`trajectory`) and its recording (`record`), which the `plant` process shell and gcs's in-process run both use."""
