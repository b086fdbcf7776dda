"""The parts of the command line ``python -m course_lib`` (its entry point is
:mod:`course_lib.__main__`, which runs a command and turns a user's mistake into one line):

* :mod:`~course_lib.cli.parser`: the options of every command, checked as they are parsed;
* :mod:`~course_lib.cli.commands`: what each command does (``list``, ``simulate``, ``evaluate``,
  ``train``, ``baseline``);
* :mod:`~course_lib.cli.agents`: the lesson and the agent a command names, checked before use;
* :mod:`~course_lib.cli.publish`: shipping a trained agent to ``pretrained/`` with its manifest entry;
* :mod:`~course_lib.cli.messages`: errors and interruptions as one line that says what to do.
"""
