"""The command lines: ``xcsf-arm`` (``main``, with the render commands of ``render``) and
``xcsf-experiments`` (``experiments``); ``_args`` holds their shared argument types and error style."""
