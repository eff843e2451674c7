"""The embedded SQLite broker's transport looks into empty queues every ``broker_polling_interval_s``
(kombu's default of one second made every stage hand-off wait up to a second); Redis needs no polling."""

from __future__ import annotations

from anatomocap.services.queue import celery_app
from anatomocap.settings import Settings


def test_the_sqlite_broker_polls_at_the_configured_interval(tmp_path):
    settings = Settings(data_dir=tmp_path)
    assert settings.broker_url.startswith("sqla+sqlite:")
    with celery_app(settings).connection_for_read() as connection:
        assert connection.transport.polling_interval == settings.broker_polling_interval_s == 0.05
    slower = Settings(data_dir=tmp_path, broker_polling_interval_s=1.0)
    with celery_app(slower).connection_for_read() as connection:
        assert connection.transport.polling_interval == 1.0


def test_redis_gets_no_polling_option(tmp_path):
    settings = Settings(data_dir=tmp_path, broker_url="redis://127.0.0.1:1/0")
    assert "polling_interval" not in celery_app(settings).conf.broker_transport_options
