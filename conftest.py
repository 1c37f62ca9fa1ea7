"""pytest set-up for the whole tree (tests/ and the packages' doctests).

netCDF4 (HDF5) must be loaded before codac: codac's extension, once loaded, makes a later
``import netCDF4`` crash the process. Loading it here first keeps any test order safe.

A shell starts a background job (``make test &``, nohup) with SIGINT ignored, and an ignored
signal stays ignored in every child: the tests that send Ctrl-C to a ``gozone`` process would
then see it shrug the signal off. The suite takes SIGINT back (Python's own handler), so its
children start with the default disposition, as they do from a terminal.
"""

import signal

try:  # pragma: no cover - depends on what is installed
    import netCDF4  # noqa: F401
except ImportError:
    pass

if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:  # pragma: no cover - how it was started
    signal.signal(signal.SIGINT, signal.default_int_handler)
