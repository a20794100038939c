"""quadarm's plant: the physics of a quadrotor carrying a serial robot arm (thesis Ch. 2, Sec. 4.1)."""

import os

__version__ = "0.1.0"

# The processes write their rerun part files without a footer on purpose (flat memory; gcs merges them at the
# end). Keep rerun's warning about that out of the user's terminal: this must be set before rerun is imported,
# and every quadarm package imports `plant` first. A RUST_LOG the user set is left alone.
os.environ.setdefault("RUST_LOG", "warn,re_log_encoding::rrd::file_sink=error")
