"""``meetmarket conformance``: run a robot agent (any language, any command) against the
protocol's rules, with a real hub and the project's own auctioneer, and say which rules it keeps.

- :mod:`.template`: the agent command template and its placeholders;
- :mod:`.scenarios`: the scripted scenario of each rule (TOML text);
- :mod:`.stage`: one rule's processes (hub, auctioneer, the agent, a read-only watcher and, for
  some rules, a raw robot the runner drives) and what the watcher recorded;
- :mod:`.rules`: the registry: id, description, scenario, script and check of every rule;
- :mod:`.runner`: runs rules in parallel, prints the table or JSON.

The ``meetmarket conformance`` subcommand is :mod:`launch_scripts.commands.conformance`.
"""
