"""quadarm's ground tool: the gcs command line, the in-process path, reports and the viewer."""

import plant  # noqa: F401  (first: sets the rerun log filter before rerun is imported)
