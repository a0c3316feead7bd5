"""The report: ``build`` assembles ``reports/`` from the files complete runs wrote
(``runs`` finds them, ``sections`` holds one module per section that makes its tables and
figures, ``context`` the rules that choose runs, ``document`` renders Markdown and HTML,
``paper`` holds the paper's own numbers). From the experiments it imports
only the names of the files they write; it runs none and recomputes no statistic."""
