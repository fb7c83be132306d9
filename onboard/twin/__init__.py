"""The run's twin on the virtual tank (docs/TWIN.md): a run's preview before it is armed
(``preview.py``), what archived onboard logs teach about the model (``identify.py``), the
simulated hull brought to what they taught (``calibrate.py``), and the object the shore is
given (``sim_twin.py``, the shore's ``shore.twin.ports.Twin``)."""
