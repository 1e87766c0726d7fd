"""The command line: one module per command, what they share (``common``), the parser
(``main``) and the console-script factory plugins use (``script``). The top layer of
the core: it uses the API and batches, and nothing below imports it."""
