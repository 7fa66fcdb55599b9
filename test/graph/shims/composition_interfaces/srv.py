"""Placeholders for the services of composition_interfaces (never called: see __init__)."""


class _Unavailable:
    """A composition service: unavailable without a real ROS 2 install."""

    class Request:
        """Unavailable."""

        def __init__(self, *args, **kwargs):
            raise RuntimeError('composition_interfaces is not installed (PyPI-only machine)')


class LoadNode(_Unavailable):
    """composition_interfaces/srv/LoadNode (unavailable)."""


class UnloadNode(_Unavailable):
    """composition_interfaces/srv/UnloadNode (unavailable)."""


class ListNodes(_Unavailable):
    """composition_interfaces/srv/ListNodes (unavailable)."""
