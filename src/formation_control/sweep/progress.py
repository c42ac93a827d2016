"""The progress bar of many trials (tqdm on stderr), shared by sweeps and the trap benchmark."""

from __future__ import annotations

from typing import IO, Any


def trial_bar(total: int, initial: int, desc: str, postfix: str, stream: IO[str]) -> Any:
    """A tqdm bar over ``total`` trials, ``initial`` already done (a resumed run), with the
    trial rate, the ETA and ``postfix``; redrawn every 0.5 s on a terminal, every 10 s
    into a file or pipe (a log stays short)."""
    from tqdm import tqdm

    live = bool(getattr(stream, "isatty", lambda: False)())
    return tqdm(
        total=total,
        initial=initial,
        desc=desc,
        unit="trial",
        file=stream,
        mininterval=0.5 if live else 10.0,
        dynamic_ncols=live,
        smoothing=0.05,
        bar_format="{desc}: {n}/{total} trials |{bar}| {percentage:3.0f} % "
        "[{elapsed}<{remaining}, {rate_fmt}{postfix}]",
        postfix=postfix,
    )
