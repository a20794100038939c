"""quadarm's flight controller: the thesis' control laws (Ch. 3) and the fcu process."""

import plant  # noqa: F401  (first: sets the rerun log filter before rerun is imported)
