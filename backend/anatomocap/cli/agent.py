"""``anatomocap agent …``: the capture agent on the rig's PC (its own settings file; HTTP to the service).

    anatomocap agent run --config agent.toml        the agent: heartbeat, commands from the web UI, delivery
    anatomocap agent record --config agent.toml --trial 12 [--frames N] [--process]
    anatomocap agent record --config agent.toml --session 4 --name "walk 2"    (creates the trial)
    anatomocap agent deliver --config agent.toml    deliver the spool's backlog and exit
    anatomocap agent status --config agent.toml     the last state the agent wrote (<spool>/status.json)

``record`` records in the foreground until the sources end, ``--frames`` frame sets, or Ctrl-C, then
delivers. Failures print ``error [type]: detail`` and exit with status 2.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from anatomocap.agent.errors import AgentError
from anatomocap.cli.errors import fails_cleanly
from anatomocap.cli.groups import command_group

if TYPE_CHECKING:
    from anatomocap.agent.runner import CaptureAgent

agent_app = command_group(no_args_is_help=True, help="The capture agent: record the rig and deliver to the service.")
ConfigOption = Annotated[Path, typer.Option("--config", "-c", help="The agent's settings file (TOML).")]


def _log(line: str) -> None:
    typer.echo(line, err=True)


def _agent(config: Path) -> CaptureAgent:
    """The agent of a settings file (the agent's modules load only for the commands that run it)."""
    from anatomocap.agent.runner import CaptureAgent
    from anatomocap.agent.settings import load_settings

    return CaptureAgent(load_settings(config), log=_log)


def _stop_on_signals(stop: threading.Event) -> None:
    def handler(_signum, _frame) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


@agent_app.command()
@fails_cleanly
def run(config: ConfigOption) -> None:
    """Run the agent until SIGINT/SIGTERM: register, heartbeat, obey start/stop, deliver the spool."""
    agent = _agent(config)
    _stop_on_signals(agent.shutdown)
    agent.run()


@agent_app.command()
@fails_cleanly
def record(
    config: ConfigOption,
    trial: Annotated[int | None, typer.Option(help="Record into this trial (of the agent's rig).")] = None,
    session: Annotated[int | None, typer.Option(help="Create the trial in this session.")] = None,
    name: Annotated[str, typer.Option(help="Name of the created trial.")] = "",
    kind: Annotated[str, typer.Option(help="Kind of the created trial: static, dynamic, validation.")] = "dynamic",
    frames: Annotated[int | None, typer.Option(min=1, help="Stop after this many frame sets.")] = None,
    process: Annotated[bool, typer.Option(help="Request processing once delivered.")] = False,
    deliver: Annotated[bool, typer.Option(help="Deliver after recording (else: leave it in the spool).")] = True,
) -> None:
    """Record one trial now (Ctrl-C stops), then deliver it; prints the sync report as JSON."""
    if (trial is None) == (session is None):
        raise AgentError("give --trial (an existing trial) or --session (to create one)",
                         problem_type="trial-required")
    agent = _agent(config)

    def interrupt(_signum, _frame) -> None:
        """Ctrl-C stops the recording (which is then delivered); otherwise it stops the agent."""
        if agent.recording:
            agent.stop_recording()
        else:
            agent.shutdown.set()

    previous = (signal.signal(signal.SIGINT, interrupt),
                signal.signal(signal.SIGTERM, lambda _s, _f: (agent.stop_recording(), agent.shutdown.set())))
    try:
        agent.connect()
        if trial is None:
            trial = agent.client.create_trial(session, name, kind)["id"]
        manifest = agent.record(trial, process=process, max_frames=frames)
        if deliver:
            agent.deliver_backlog()
    finally:
        agent.client.close()
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])
    typer.echo(json.dumps({"trial_id": trial, "stopped_reason": manifest["stopped_reason"],
                           "sync": manifest["sync"]}, indent=2))


@agent_app.command(name="deliver")
@fails_cleanly
def deliver_command(config: ConfigOption) -> None:
    """Deliver every recording waiting in the spool, then exit."""
    agent = _agent(config)
    _stop_on_signals(agent.shutdown)
    try:
        agent.connect()
        delivered = agent.deliver_backlog()
    finally:
        agent.client.close()
    typer.echo(json.dumps({"delivered": [m["trial_id"] for m in delivered]}))


@agent_app.command()
@fails_cleanly
def status(config: ConfigOption) -> None:
    """The state the agent last wrote into its spool."""
    from anatomocap.agent.runner import STATUS_FILE
    from anatomocap.agent.settings import load_settings

    settings = load_settings(config)
    path = settings.spool_dir / STATUS_FILE
    if not path.is_file():
        raise AgentError(f"no status yet at {path}: the agent has not run with this spool",
                         problem_type="no-status")
    typer.echo(path.read_text())


if __name__ == "__main__":
    sys.exit(agent_app())
