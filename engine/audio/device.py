"""Open the audio service on whatever this machine can play through, or on silence.

No audio device, no display for ``pyglet.media`` to import with, only pyglet's silent
driver, or sound turned off: each gives a silent service and one info line saying which,
never an exception, so a game (and CI, and a headless still) runs the same everywhere.
"""

from __future__ import annotations

import logging

from engine.audio.backend import SilentBackend
from engine.audio.pyglet_backend import PygletBackend, load_media
from engine.audio.service import Audio
from engine.resources.finder import AssetFinder

log = logging.getLogger(__name__)


def open_audio(finder: AssetFinder, enabled: bool = True) -> Audio:
    """An :class:`Audio` playing through ``pyglet.media``, or a silent one (logged once)."""
    if not enabled:
        reason: str | None = "sound is turned off"
        media = None
    else:
        media, reason = load_media()
    if media is None or reason is not None:
        reason = reason or "pyglet.media is not available"
        log.info("sound is silent: %s", reason)
        return Audio(finder, SilentBackend(), reason=reason)
    log.debug("sound plays through pyglet.media (%s)", type(media.get_audio_driver()).__name__)
    return Audio(finder, PygletBackend(media))
