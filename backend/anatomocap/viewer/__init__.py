"""The review viewer: one viser server; each browser client gets the scene of the trial named in its
websocket URL, after the same session-cookie check as the API (``anatomocap.viewer.server``)."""
