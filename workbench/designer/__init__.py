"""The browser designer (``python -m workbench designer``): its server, page, model and views.

The model calls the library's design functions and keeps their result objects; nothing here
imports the command line (the command line is one more client of the same functions).
"""
