"""The adversarial campaign of issue #15: bad inputs to every public function,
class and subcommand, each run in a forked child with a time and memory limit.

``pytest tests/adversarial`` or ``python -m tests.adversarial --json out.json``;
see ``README.md`` in this directory.
"""
