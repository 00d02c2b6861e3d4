"""The optional C extension (``jaxmrta.paths._bfs``, breadth-first depths without the GIL);
everything else is in ``pyproject.toml``.  Without a C compiler the build skips it and the
package falls back to scipy's searches (same tables)."""

from setuptools import Extension, setup

setup(ext_modules=[Extension("jaxmrta.paths._bfs", ["jaxmrta/paths/_bfs.c"],
                             extra_compile_args=["-O3"], optional=True)])
