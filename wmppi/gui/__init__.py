"""``wmppi gui``: a browser page that tunes a task live while it plans (the ``gui`` extra: viser).

Importing this package imports no viser; :mod:`wmppi.gui.server` does.
"""

__all__: list[str] = []
