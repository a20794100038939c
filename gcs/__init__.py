"""quadarm's ground tool: the gcs command line, the in-process path, reports and the viewer."""

import plant  # noqa: F401  (the layer below; each entry point sets rerun's log filter: plant.runtime.cache.setup)
