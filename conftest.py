"""pytest set-up for the whole tree (tests/ and the packages' doctests).

netCDF4 (HDF5) must be loaded before codac: codac's extension, once loaded, makes a later
``import netCDF4`` crash the process. Loading it here first keeps any test order safe.
"""

try:  # pragma: no cover - depends on what is installed
    import netCDF4  # noqa: F401
except ImportError:
    pass
