"""Controller plugins: a user's :class:`~autopilot.laws.controllers.base.Controller` subclass in
the user's own package, found through the entry-point group :data:`ENTRY_POINT_GROUP` or named
as ``package.module:ClassName`` (docs/plugins.md).

An entry point reads, in the plugin's pyproject.toml::

    [project.entry-points."difftraj_sitl.controllers"]
    my-pd = "my_controller.pd:PdController"    # the entry point's name is the controller's name

:func:`load_entry_points` installs every one of the group into the registry (once per process;
a broken or colliding one raises :class:`PluginError` naming it: the processes refuse to start).
:func:`resolve` turns what a user typed (a controller name or ``module:Class``) into a controller
name, installing the class when needed. Pure of sockets and clocks; it imports the user's code.
"""

from __future__ import annotations

import importlib
from importlib import metadata

from autopilot.laws.controllers import registry
from autopilot.laws.controllers.registry import PluginError

ENTRY_POINT_GROUP = "difftraj_sitl.controllers"
_loaded_entry_points = False


def load_class(spec: str, source: str | None = None) -> type:
    """The class ``package.module:ClassName`` names (PluginError when it cannot be imported)."""
    source = source or spec
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise PluginError(f"controller plugin {source}: expected package.module:ClassName")
    obj: object
    try:
        obj = importlib.import_module(module_name)
    except Exception as exc:  # the user's module may raise anything while importing
        why = f"{type(exc).__name__}: {exc}"
        raise PluginError(f"controller plugin {source}: cannot import {module_name}: {why}") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise PluginError(f"controller plugin {source}: {module_name} has no {attr}") from None
    if not isinstance(obj, type):
        raise PluginError(f"controller plugin {source}: {spec} is not a class")
    return obj


def install_spec(spec: str) -> str:
    """Install the class ``package.module:ClassName``; its controller name."""
    return registry.install(load_class(spec), spec).name


def load_entry_points(*, force: bool = False) -> tuple[str, ...]:
    """Install every controller of the entry-point group; their names. Done once per process
    (``force`` reads the group again)."""
    global _loaded_entry_points
    if _loaded_entry_points and not force:
        return ()
    names = []
    for ep in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        source = f"entry point {ep.name} = {ep.value}" + (f" of {ep.dist.name}" if ep.dist is not None else "")
        cls = load_class(ep.value, source)
        if getattr(cls, "name", None) != ep.name:
            cls_name = getattr(cls, "name", None)
            raise PluginError(
                f"controller plugin {source}: the entry point's name must be the class's name {cls_name!r}"
            )
        names.append(registry.install(cls, source).name)
    _loaded_entry_points = True
    return tuple(names)


def resolve(text: str) -> str:
    """A controller name from a name or ``package.module:ClassName`` (installed when needed);
    entry points are loaded first. ValueError / PluginError naming what is wrong."""
    load_entry_points()
    if ":" in text:
        return install_spec(text)
    registry.controller_class(text)  # ValueError listing the known ones
    return text


def load_plugins(specs=()) -> tuple[str, ...]:
    """The entry points, then each ``module:Class`` of ``specs``; the names installed by specs."""
    load_entry_points()
    return tuple(resolve(s) for s in specs)
