#!/usr/bin/python3
"""Every relative link of the documentation resolves (Debian's /usr/bin/python3, stdlib only).

    doc_links.py ROOT FILE_OR_FOLDER...

Reads each Markdown file named (a folder: every *.md under it, relative to ROOT), takes every
inline link `[text](target)` whose target is neither a URL nor an anchor of the same page, and
checks that the target (its #anchor dropped) exists relative to the file. Run on the source tree
and on an installed doc folder (tests/install/install_paths.cmake), so a moved document or a
flattened install shows as the links it breaks. Exit 0: all resolve; 1: the broken ones listed;
64: bad arguments.
"""
import os
import re
import sys

LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
EXTERNAL = re.compile(r"^[a-z][a-z0-9+.-]*:", re.IGNORECASE)  # http:, https:, file:, man:, mailto:


def markdown_files(root, names):
    for name in names:
        path = os.path.join(root, name)
        if os.path.isdir(path):
            for d, _, files in sorted(os.walk(path)):
                yield from (os.path.join(d, f) for f in sorted(files) if f.endswith(".md"))
        elif os.path.isfile(path):
            yield path
        else:
            raise FileNotFoundError(path)


def broken_links(path):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    # Code spans and blocks hold examples, not links.
    text = re.sub(r"```.*?```", "", text, flags=re.DOTALL)
    text = re.sub(r"`[^`\n]*`", "", text)
    for target in LINK.findall(text):
        if EXTERNAL.match(target) or target.startswith("#"):
            continue
        file_part = target.split("#", 1)[0]
        if not os.path.exists(os.path.normpath(os.path.join(os.path.dirname(path), file_part))):
            yield target


def main(argv):
    if len(argv) < 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 64
    root = argv[1]
    try:
        files = list(markdown_files(root, argv[2:]))
    except FileNotFoundError as e:
        print(f"doc_links: no such file or folder: {e}", file=sys.stderr)
        return 64
    broken = [(os.path.relpath(p, root), t) for p in files for t in broken_links(p)]
    for page, target in broken:
        print(f"doc_links: {page}: the link to {target} does not resolve")
    print(f"doc_links: {len(files)} files under {root}, {len(broken)} broken links")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
