"""File formats of gait labs: OpenSim Storage (``.mot``/``.sto``), ExternalLoads ``.xml``, CSV,
MATLAB ``.mat``; a run's exports (:mod:`biped_pin.io.export`), OpenSim's coordinate names
(:mod:`biped_pin.io.coordinates`).

Readers keep the numbers as written (units and frames are converted by the caller, who knows
what the columns mean) and raise :class:`~biped_pin.errors.DataFileError` on a malformed file.
"""

from biped_pin.io.csv_table import read_csv_table, write_csv_table
from biped_pin.io.external_loads import ExternalForce, ExternalLoads, read_external_loads
from biped_pin.io.matlab import write_mat
from biped_pin.io.storage import StorageTable, read_storage, write_storage

__all__ = [
    "ExternalForce",
    "ExternalLoads",
    "StorageTable",
    "read_csv_table",
    "read_external_loads",
    "read_storage",
    "write_csv_table",
    "write_mat",
    "write_storage",
]
