"""
The surviving mutants of the last ``scripts/mutation`` run, by kind, into ``docs/mutants.txt``.

Run from the checkout after ``scripts/mutation`` (it reads ``mutants/``); prints the score.
Each survivor is sorted by its diff's one changed line into a kind, and each kind carries the
one line that says why its mutants survive.
"""

from __future__ import annotations

import re
import sys
from collections import Counter
from pathlib import Path

from mutmut.mutation.data import SourceFileMutationData
from mutmut.mutation.diff_apply import get_diff_for_mutant
from mutmut.stats import status_by_exit_code
from mutmut.utils.file_utils import walk_mutatable_files

ROOT = Path(__file__).resolve().parents[1]

#: kind: (why its mutants survive, in one line)
KINDS = {
    'boundary': 'equivalent: a comparison flipped where both branches give the same value at '
                'the boundary (>= vs > at exact equality)',
    'message': "an error's or a log line's words: the tests check the name, the value and the "
               "constraint's key fragment, not every word",
    'string': 'a string literal the core tests do not read back (a label, a default name)',
    'tolerance': 'a tolerance of 1e-9 or a tiny epsilon scaled: the tests\' times and values '
                 'are exact, the other side of it never comes',
    'number': 'a constant moved where the answer does not depend on it to the tests\' '
              'precision, or a default the tests override',
    'other': 'a test gap, not an equivalent mutant: listed for the next tests',
}


def kind_of(diff: str) -> str:
    """Return the kind of the mutant whose unified diff is ``diff``."""
    minus = [line[1:] for line in diff.splitlines() if line.startswith('-')
             and not line.startswith('---')]
    plus = [line[1:] for line in diff.splitlines() if line.startswith('+')
            and not line.startswith('+++')]
    before, after = ' '.join(minus), ' '.join(plus)
    if re.search(r'raise |Error\(|_say\(|warn|log', before):
        return 'message'
    unflipped = re.sub(r'[<>]=?', '<', after)
    if re.sub(r'[<>]=?', '<', before) == unflipped and before != after:
        return 'boundary'
    if re.sub(r"'[^']*'|\"[^\"]*\"", "''", before) == re.sub(r"'[^']*'|\"[^\"]*\"", "''",
                                                             after):
        return 'string'
    if re.search(r'1e-(9|1[0-5])|1\.000000001e-', before + after):
        return 'tolerance'
    if re.sub(r'\d+\.?\d*(e-?\d+)?', '0', before) == re.sub(r'\d+\.?\d*(e-?\d+)?', '0', after):
        return 'number'
    return 'other'


def main() -> int:
    """Write ``docs/mutants.txt``; print the score."""
    survivors: list[tuple[str, str, str]] = []         # kind, name, diff
    counts: Counter = Counter()
    for path in walk_mutatable_files():
        data = SourceFileMutationData(path=path)
        data.load()
        for name, code in data.exit_code_by_key.items():
            status = status_by_exit_code[code]
            counts[status] += 1
            if status == 'survived':
                diff = get_diff_for_mutant(name, path=path)
                survivors.append((kind_of(diff), name, diff))
    killed = counts['killed'] + counts['timeout']
    judged = killed + counts['survived']
    score = 100.0 * killed / max(1, judged)
    by_kind = Counter(k for k, _, _ in survivors)
    lines = ['# Surviving mutants of scripts/mutation (mutmut 3.8.1), by kind; see '
             'docs/testing.md', '',
             f'{judged} mutants judged: {killed} killed (incl. {counts["timeout"]} time-outs), '
             f'{counts["survived"]} survived: {score:.1f} %; '
             f'{counts["no tests"]} on lines no selected test reaches, '
             f'{counts["not checked"]} not run (the run was stopped).', '']
    for kind, why in KINDS.items():
        if not by_kind[kind]:
            continue
        lines += [f'## {kind} ({by_kind[kind]}): {why}', '']
        for k, name, diff in sorted(survivors):
            if k == kind:            # one line a survivor: its name and its changed line
                changed = [d[1:].strip() for d in diff.splitlines()[2:] if d[:1] == '+']
                lines.append(f'{name.replace("asrc_ros.", "")}: {" / ".join(changed)[:160]}')
        lines.append('')
    (ROOT / 'docs' / 'mutants.txt').write_text('\n'.join(lines))
    print(f'{judged} judged, {killed} killed, {counts["survived"]} survived: {score:.1f} %; '
          + ', '.join(f'{k} {by_kind[k]}' for k in KINDS if by_kind[k]))
    by_file = Counter(name.split('.x')[0].split('.xǁ')[0] for _, name, _ in survivors)
    print('survivors by module: ' + ', '.join(f'{m.replace("asrc_ros.", "")} {n}'
                                              for m, n in by_file.most_common()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
