"""Completion sound of the robot task: a generated WAV, played only where an audio device exists.

Playing never blocks the caller and never raises: the goal_done event is what counts, the sound is
feedback for a human watching a live demo.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import wave
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

SAMPLE_RATE_HZ = 22050


def chime_samples(duration_s: float = 0.35, tones_hz: tuple[float, float] = (880.0, 1320.0),
                  sample_rate_hz: int = SAMPLE_RATE_HZ) -> NDArray[np.int16]:
    """Two rising tones with a short fade in/out, int16 mono samples."""
    n = int(round(duration_s * sample_rate_hz))
    t = np.arange(n) / sample_rate_hz
    freq = np.where(t < duration_s / 2.0, tones_hz[0], tones_hz[1])
    phase = 2.0 * np.pi * np.cumsum(freq) / sample_rate_hz
    envelope = np.minimum(1.0, np.minimum(t, duration_s - t) / 0.02)
    samples: NDArray[np.int16] = np.round(0.4 * 32767 * envelope * np.sin(phase)).astype(np.int16)
    return samples


def write_chime(cache_dir: Path, name: str = "goal_done.wav") -> Path:
    """Write (or reuse) the chime WAV in ``cache_dir``; returns its path."""
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    path = cache_dir / name
    if not path.exists():
        tmp = path.with_suffix(".tmp")
        with wave.open(str(tmp), "wb") as out:
            out.setnchannels(1)
            out.setsampwidth(2)
            out.setframerate(SAMPLE_RATE_HZ)
            out.writeframes(chime_samples().tobytes())
        tmp.replace(path)
    return path


def audio_player() -> list[str] | None:
    """Command prefix of a usable player, or None when there is no player or no audio device."""
    pulse = bool(os.environ.get("PULSE_SERVER")) or Path(os.environ.get("XDG_RUNTIME_DIR", "/nonexistent"), "pulse", "native").exists()
    if pulse and shutil.which("paplay"):
        return ["paplay"]
    if Path("/dev/snd").is_dir() and any(Path("/dev/snd").glob("pcmC*D*p")) and shutil.which("aplay"):
        return ["aplay", "-q"]
    return None


def play(path: Path, player: list[str] | None) -> bool:
    """Start playing ``path`` in the background; False (and nothing else) if that is not possible."""
    if player is None:
        return False
    try:
        subprocess.Popen([*player, str(path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return False
    return True
