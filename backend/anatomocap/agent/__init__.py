"""The capture agent: records synchronised frames from the rig and pushes them to the service over HTTP."""
