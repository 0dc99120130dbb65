"""procmem: robots that learn procedures by watching people.

The package is layered: ``procmem.core`` holds the pure algorithms (numpy, OpenCV, scikit-learn;
no I/O), ``procmem.messages``/``procmem.codec`` the typed wire format, ``procmem.bus`` and
``procmem.recording`` the Zenoh and MCAP shell, and one module per service process.
"""

__version__ = "0.1.0"
