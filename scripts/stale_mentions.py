#!/usr/bin/env python3
"""Lists comments and docs that name a file the repository does not have.

Every `name.(h|cc|md|js|json|py|mjs)` mentioned in a comment (C++/JS `//` and `/* */`, Python and
CMake `#`) or anywhere in a Markdown file is looked up among `git ls-files`: as written (from the
repository root), relative to the mentioning file, or as the tail of a tracked path. Files the
build generates (build/generated/*.h) count as present. Prints `file:line: name` for each miss
and exits 1 when there is any.

Usage: scripts/stale_mentions.py [path prefix ...]   (default: the whole tree)
"""
import os
import re
import subprocess
import sys

MENTION = re.compile(r'(?<![\w./-])((?:\.\./|\./)?[A-Za-z0-9_][A-Za-z0-9_./-]*\.(?:h|cc|md|js|json|py|mjs))(?![\w/])')
GENERATED = {'wmrlab_source_dir.h', 'wmrlab_binary_path.h', 'wmrlab_version.h', 'wmrlab_git_revision.h'}
# Names of the user's own files in usage lines, and words that only look like file names.
EXAMPLES = {'scenario.json', 'my-scenario.json', 'sweep.json', 'batch.json', 'FILE.json', 'Node.js', 'DIR/package-lock.json',
            'wmrlab-openapi.json'}
# Files of other public repositories that our comments cite as the specification they follow.
FOREIGN = {'docs/spec.md',  # foxglove/ws-protocol
           'docs/specification/README.md'}  # foxglove/mcap
# npm's own record of an install, written by `npm ci` into node_modules/ (never tracked).
NPM_RECORD = 'node_modules/.package-lock.json'
STRING = re.compile(r'"(?:\\.|[^"\\])*"' + "|'(?:\\\\.|[^'\\\\])*'")
SKIP_DIRS = ('node_modules/', 'build/', 'third_party/')


def comment_lines(path, text):
    """Yields (line number, text of the comment parts) for one file."""
    if path.endswith('.md'):
        for number, line in enumerate(text.splitlines(), 1):
            yield number, line
        return
    hash_comments = path.endswith(('.py', '.txt', '.cmake', '.sh')) or os.path.basename(path) in ('start', 'setup')
    in_block = False
    for number, line in enumerate(text.splitlines(), 1):
        if hash_comments:
            if '#' in line:
                yield number, line[line.index('#'):]
            continue
        parts = []
        rest = line if in_block else STRING.sub('""', line)
        while rest:
            if in_block:
                end = rest.find('*/')
                parts.append(rest if end < 0 else rest[:end])
                if end < 0:
                    break
                in_block, rest = False, rest[end + 2:]
                continue
            slash, block = rest.find('//'), rest.find('/*')
            if slash >= 0 and (block < 0 or slash < block):
                if rest[:slash].endswith(':'):  # a URL's "://"
                    rest = rest[slash + 2:]
                    continue
                parts.append(rest[slash + 2:])
                break
            if block >= 0:
                in_block, rest = True, rest[block + 2:]
                continue
            break
        if parts:
            yield number, ' '.join(parts)


def main(prefixes):
    root = subprocess.check_output(['git', 'rev-parse', '--show-toplevel'], text=True).strip()
    os.chdir(root)
    files = subprocess.check_output(['git', 'ls-files'], text=True).split('\n')
    files = [f for f in files if f and not f.startswith(SKIP_DIRS) and '/node_modules/' not in f]
    tracked = set(files)
    tails = {}
    for f in files:
        parts = f.split('/')
        for i in range(len(parts)):
            tails.setdefault('/'.join(parts[i:]), f)
    misses = 0
    for path in files:
        if prefixes and not path.startswith(tuple(prefixes)):
            continue
        if not path.endswith(('.h', '.cc', '.js', '.mjs', '.py', '.md', '.txt', '.cmake')) and \
                os.path.basename(path) not in ('start', 'setup'):
            continue
        try:
            text = open(path, encoding='utf-8').read()
        except (UnicodeDecodeError, FileNotFoundError):
            continue
        for number, comment in comment_lines(path, text):
            for match in MENTION.finditer(comment):
                name = match.group(1).rstrip('.')
                if name in EXAMPLES or name in FOREIGN or name.startswith('_'):
                    continue
                if 'http' in comment[max(0, match.start() - 40):match.start()] and '://' in comment:
                    continue
                relative = os.path.normpath(os.path.join(os.path.dirname(path), name))
                if name in tracked or relative in tracked or name.lstrip('./') in tails or \
                        os.path.basename(name) in GENERATED or name.endswith(NPM_RECORD):
                    continue
                print(f'{path}:{number}: {name}')
                misses += 1
    return 1 if misses else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
