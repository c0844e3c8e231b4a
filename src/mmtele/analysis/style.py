"""The one style sheet of every HTML report (a run's, the estimator study's, the delay study's),
with the marks that say good and bad: a cell of class ``good`` (green) or ``bad`` (red, bold)
meets or misses the criterion its report states beside the table."""

CSS = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em;
       color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.92em; }
td, th { border: 1px solid #ccc; padding: 4px 10px; text-align: right; }
td:first-child, th:first-child { text-align: left; }
th { background: #f3f3f3; }
figure { margin: 1.5em 0; } img { max-width: 100%; }
figcaption { font-size: 0.8em; color: #666; }
code { background: #f5f5f5; padding: 0 3px; }
.good { color: #17663a; background: #e9f6ee; }
.bad { color: #b00; background: #fbeaea; font-weight: bold; }
.note { font-size: 0.85em; color: #555; }
.nm { color: #777; font-style: italic; }
.warnings { border-left: 5px solid #b00; background: #fdf3f3; padding: 0.3em 1em; margin: 1em 0; }
.warnings li { margin: 0.2em 0; }
"""

__all__ = ["CSS"]
