"""The library functions behind the CLI commands, with their console output: each module
loads, runs through :mod:`biooc.pipeline` or the sweep executors, writes and summarises.

- :mod:`.console`: the shared rich console, Ipopt's progress line, output file names;
- :mod:`.simulate`: ``biooc simulate``;
- :mod:`.solve`: ``biooc solve`` (one start or K starts);
- :mod:`.compare`: ``biooc compare``;
- :mod:`.report`: ``biooc report`` and ``biooc export``; :mod:`.check`: ``biooc check``;
- :mod:`.muscles`: ``biooc muscles``; :mod:`.cache`: ``biooc cache info``.
"""
