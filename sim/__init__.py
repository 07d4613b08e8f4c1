"""sim: reference paths, human-like pilot models and closed-loop experiments."""
