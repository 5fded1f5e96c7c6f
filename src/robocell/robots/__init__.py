"""robocell.robots: the catalog of real industrial robots (data file + loader) and URDF tables.

    from robocell.robots import catalog
    catalog.load_catalog() -> dict[str, RobotSpec]
    catalog.get_spec("abb_irb2400") -> RobotSpec
"""
from robocell.robots import catalog
from robocell.robots.catalog import RobotSpec, default_setup, get_spec, load_catalog

__all__ = ["catalog", "RobotSpec", "get_spec", "load_catalog", "default_setup"]
