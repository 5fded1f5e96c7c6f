"""robocell.viewer: the plan replayed in 3D in the browser (optional dependency: viser).

    from robocell.viewer import serve
    viewer = serve(plan, station, block=False)   # http://127.0.0.1:8080
    viewer.show(3.2); viewer.stop()

`Replay` and `shared_volumes` (what is shown at a time t) need no viser.
"""
from robocell.viewer.replay import Replay, SharedVolume, shared_volumes


def serve(*args, **kwargs):
    """Start the viewer (see robocell.viewer.app.serve); BackendNotAvailable without viser."""
    from robocell.viewer.app import serve as _serve
    return _serve(*args, **kwargs)


__all__ = ["serve", "Replay", "SharedVolume", "shared_volumes"]
