"""
Reproductions of the thesis's experiments, run by ``latent-control-experiment``.

Every module here that defines ``add_commands(subparsers)`` contributes subcommands;
each subcommand's function takes the parsed arguments and returns a JSON-serialisable
dict, which the command line prints (and writes to ``--json`` when given).
"""
