"""The plants: ``base`` (the family and its registry) and one module per plant.

Importing the package imports every module of it, so each plant registers itself before any
of its registry's users reads it.
"""

import importlib
import pkgutil

for _module in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
    importlib.import_module(f'{__name__}.{_module.name}')
