"""Bundled propeller data of jaxprop, installed as the package `jaxprop._bundled` (see data/README.md)."""
