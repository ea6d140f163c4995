"""The subcommands of the ``ishm`` command line, one module each.

Every module holds its command's parser (``add_parser(sub)``, which also sets the
function that runs it) and that run function; :mod:`ishm.cli` builds the
top-level parser from them and dispatches.  :mod:`ishm.commands._common` holds
what they share: the parser classes, the exit statuses, option types and the
progress bar; :mod:`ishm.commands._inputs` the crossing-input options of
identify, map and coherence.  Heavy modules are imported inside the run
functions, so building the parser (``ishm --version``) stays fast.
"""
