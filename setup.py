"""The optional C extensions (``jaxmrta.paths._bfs``, breadth-first depths without the GIL;
``jaxmrta.decentral._flood``, CBAA's lossless consensus bid by bid); everything else is in
``pyproject.toml``.  Without a C compiler the build skips them and the package falls back to
scipy's searches and NumPy (same tables, same lists)."""

from setuptools import Extension, setup

setup(ext_modules=[Extension("jaxmrta.paths._bfs", ["jaxmrta/paths/_bfs.c"],
                             extra_compile_args=["-O3"], optional=True),
                   Extension("jaxmrta.decentral._flood", ["jaxmrta/decentral/_flood.c"],
                             extra_compile_args=["-O3"], optional=True)])
