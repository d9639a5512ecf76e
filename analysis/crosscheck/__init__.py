"""The drum in a third code: LIGGGHTS 3.8.0 (Debian) at chosen design points, measured with the project's own
angle, steady-state and flow code, as a referee for YADE's (docs/crosscheck.md)."""
