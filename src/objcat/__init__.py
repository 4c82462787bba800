"""objcat: recognise object classes from depth sensors.

Two published systems joined in one library: plane-based relational categorisation
(Farid & Sammut 2014) and classification from CAD models with the spherical harmonic
descriptor (Wohlkinger & Vincze 2010). See docs/ and ../shared/DESIGN.md.
"""

__version__ = "0.1.0"

import os as _os  # noqa: E402

# numba tries TBB first and warns when the installed TBB is too old; OpenMP (libgomp,
# installed by scripts/setup.sh) is as good for our kernels, and the fallback order stays.
_os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")

from objcat.threads import limit_numba  # noqa: E402

limit_numba()  # one thread per Dask worker process, as OMP_NUM_THREADS says (objcat.threads)

from typing import TYPE_CHECKING  # noqa: E402

from objcat.errors import InputError, ObjcatError  # noqa: E402
from objcat.lazy import lazy_exports  # noqa: E402

if TYPE_CHECKING:
    from objcat.cloud import Cloud

__all__ = ["Cloud", "InputError", "ObjcatError", "__version__"]

__getattr__, __dir__ = lazy_exports(__name__, {"Cloud": "objcat.cloud"})
