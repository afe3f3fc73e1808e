"""A Markdown report as one HTML page beside it, for a browser: its tables and code as the
Markdown has them, its plots shown inline (the PNGs beside it, by relative path)."""

from pathlib import Path

STYLE = """body { font-family: sans-serif; max-width: 60rem; margin: 2rem auto; line-height: 1.4; }
table { border-collapse: collapse; } th, td { border: 1px solid #ccc; padding: 0.2rem 0.5rem; }
td { text-align: right; } pre { background: #f5f5f5; padding: 0.5rem; overflow-x: auto; }
img { max-width: 100%; }"""


def write_html(markdown_path):
    """Write ``markdown_path`` (a report.md) as the page of the same name ending .html;
    returns its path."""
    import markdown

    path = Path(markdown_path)
    body = markdown.markdown(path.read_text(), extensions=['tables', 'fenced_code'])
    page = path.with_suffix('.html')
    page.write_text(f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
                    f'<title>{path.stem}</title>\n<style>\n{STYLE}\n</style>\n</head>\n'
                    f'<body>\n{body}\n</body>\n</html>\n')
    return page
