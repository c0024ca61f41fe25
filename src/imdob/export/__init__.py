"""Export of the designed digital controller to the machine that runs the robot.

* :mod:`imdob.export.runtime` -- the controller as a Python object with ``reset()`` and
  ``step(...)``; the sampled-data simulation runs this very object, so the exported law is
  the verified one;
* :mod:`imdob.export.design` -- :func:`~imdob.export.design.export_controller`: the scenario's
  controller at its rate, discretization and delay as an
  :class:`~imdob.export.design.ExportedController` (signals, units, step equations, the
  per-joint discrete state-space blocks, python-control ``StateSpace`` objects);
* :mod:`imdob.export.c_code` -- the C99 header and source (no allocation, ``<math.h>`` and
  ``<string.h>`` only);
* :mod:`imdob.export.yaml_io` -- the ros2_control-style YAML of the parameters (written and
  read back without PyYAML);
* :mod:`imdob.export.figures` -- the figure of an export.

Nothing is imported here: the observers import :mod:`imdob.export.runtime` (a lower layer
than the rest of this package).
"""
