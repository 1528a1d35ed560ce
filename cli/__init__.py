"""The `uvms` command: composes the study commands (`sim`) and the console (`backend`).

It sits above both packages so that `sim` imports nothing of `backend`; each subcommand group
lives in its own module with a `register(subparsers)` function.
"""
