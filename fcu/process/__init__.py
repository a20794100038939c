"""The `fcu` process: the shell (`cli`) and its command-line values (`options`), its ground links and outbox
(`ground_side`, `outbox`) and the MAVLink log it can write (`tlog`); its recording is `fcu.record`."""
