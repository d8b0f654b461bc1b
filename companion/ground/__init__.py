"""`companion ground MISSION`: the rescue team's live view of the search, in a browser.

`plan` (the mission's plan as the page draws it), `view` (what the ground knows of each drone
and victim, from validated MQTT messages), `bridge` (MQTT to the page's WebSocket, and the
operator's commands back), `auth` (the `--secure` login), `server` (the aiohttp application),
`cli`. The page and its vendored libraries are in `static/`.
"""
