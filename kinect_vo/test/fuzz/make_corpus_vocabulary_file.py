#!/usr/bin/env python3
"""Writes the committed seed corpus of vocabulary_file_fuzzer (corpus/vocabulary_file): small vocabulary files in
binary_vocabulary.h's format (written here independently of the C++ writer) and the known bad ones. Each input is
one flag byte (bit 0: the fuzzer rewrites the trailing checksum, so damaged structure gets past the checksum)
followed by the file."""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, 'corpus', 'vocabulary_file')


def fnv1a(data):
    h = 1469598103934665603
    for b in data:
        h ^= b
        h = (h * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def vocabulary(k, levels, nodes, version=1, descriptor_bytes=32, node_count=None, word_count=None):
    """nodes: (parent, leaf, descriptor byte value, weight) in breadth-first order."""
    words = sum(1 for n in nodes if n[1])
    body = b'KVBOWVOC' + struct.pack('<6I', version, k, levels, descriptor_bytes,
                                     len(nodes) if node_count is None else node_count,
                                     words if word_count is None else word_count)
    for parent, leaf, value, weight in nodes:
        body += struct.pack('<IB', parent, leaf) + bytes([value]) * 32 + struct.pack('<f', weight)
    return body + struct.pack('<Q', fnv1a(body))


def tree(k, levels):
    """A full tree of branching k and depth levels, leaves weighted 0.5, 1.0, ..."""
    nodes, frontier, index = [], [0], 0
    for level in range(levels):
        nxt = []
        for parent in frontier:
            for c in range(k):
                index += 1
                leaf = level == levels - 1
                nodes.append((parent, 1 if leaf else 0, (index * 37) & 0xff, 0.5 * (index % 5) if leaf else 0.0))
                nxt.append(index)
        frontier = nxt
    return nodes


def main():
    os.makedirs(OUT, exist_ok=True)
    good = vocabulary(2, 3, tree(2, 3))
    seeds = {
        'k2_l3': b'\x00' + good,
        'k3_l2': b'\x00' + vocabulary(3, 2, tree(3, 2)),
        # A shallower leaf beside deeper ones (a cluster that could not be split further).
        'uneven': b'\x00' + vocabulary(2, 2, [(0, 1, 1, 0.7), (0, 0, 2, 0.0), (2, 1, 3, 0.1), (2, 1, 4, 0.2)]),
        'truncated': b'\x00' + good[:-9],
        'wrong_magic': b'\x00' + b'X' + good[1:],
        'huge_count': b'\x01' + vocabulary(10, 8, tree(2, 1), node_count=0xFFFFFFFF),
        'parent_forward': b'\x01' + vocabulary(2, 2, [(0, 0, 1, 0.0), (0, 1, 2, 1.0), (5, 1, 3, 1.0)]),
        'too_many_children': b'\x01' + vocabulary(2, 2, [(0, 1, 1, 1.0), (0, 1, 2, 1.0), (0, 1, 3, 1.0)]),
        'nan_weight': b'\x01' + vocabulary(2, 1, [(0, 1, 1, float('nan')), (0, 1, 2, 1.0)]),
    }
    for name, data in seeds.items():
        with open(os.path.join(OUT, name), 'wb') as f:
            f.write(data)


if __name__ == '__main__':
    main()
