"""The workers look into the embedded SQLite broker's empty queues every ``broker_polling_interval_s``
(kombu's default of one second made every stage hand-off wait up to a second), without handing the interval
to SQLAlchemy (that transport passes every transport option to ``create_engine``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from anatomocap.settings import Settings

_WORKER_VIEW = """
import json
from anatomocap_workers.app import app
with app.connection_for_read() as connection:
    channel = connection.default_channel  # opens the SQLite broker: create_engine with the options
    print(json.dumps({"polling_interval": connection.transport.polling_interval,
                      "options": sorted(app.conf.broker_transport_options)}))
"""


def _worker_view(tmp_path, **environment) -> dict:
    env = {**os.environ, "ANATOMOCAP_DATA_DIR": str(tmp_path), **environment}
    env.pop("ANATOMOCAP_BROKER_URL", None)
    done = subprocess.run([sys.executable, "-c", _WORKER_VIEW], capture_output=True, text=True, env=env,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_a_worker_polls_the_sqlite_broker_at_the_setting(tmp_path):
    assert _worker_view(tmp_path)["polling_interval"] == Settings().broker_polling_interval_s == 0.05
    view = _worker_view(tmp_path, ANATOMOCAP_BROKER_POLLING_INTERVAL_S="0.5")
    assert view["polling_interval"] == 0.5
    assert "polling_interval" not in view["options"]

