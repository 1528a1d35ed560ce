"""Recorded sessions: storage (`store`), the background writer (`writer`), exports (`export`)
and the session metadata (`meta`). See docs/recording.md for the format and its reasons."""
