"""Plant fitting: rational + delay models of measured responses, and flat coupling matrices.

Kernels (pure functions of frequency-normalised arrays) live in :mod:`.vectfit`, :mod:`.nls`,
:mod:`.order`, :mod:`.weights` and :mod:`.delay`; :func:`fit_plant` and
:func:`fit_coupling_matrix` orchestrate them.
"""

from nestdesign.fit.core import fit_plant
from nestdesign.fit.coupling import fit_coupling_matrix

__all__ = ["fit_plant", "fit_coupling_matrix"]
