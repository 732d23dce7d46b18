"""server: the web side of the spring-mass walker, one package per concern.

`app` (create_app: mounts `api` and `dashboard` on one port), `api` (the REST contract),
`dashboard` (the page, its panels, the 3D scene), `figures` (the assignment's figures as Plotly
dicts, shared by `dashboard` and `report`), `report` (`walker report`), `cli` (`walker`). Imports
point one way: cli -> app, api, dashboard, report -> figures -> walker_core.
"""
