"""The run's twin at the station (docs/TWIN.md): what the station needs of it (``ports.py``,
implemented on the virtual tank by ``onboard/twin`` and given to ``create_app`` by the
composition root, ``shore/cli``), and the preview jobs that run it off the event loop
(``jobs.py``)."""
