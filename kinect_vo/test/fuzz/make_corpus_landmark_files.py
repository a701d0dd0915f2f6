#!/usr/bin/env python3
"""Writes the committed seed corpus of landmark_files_fuzzer (corpus/landmark_files): a PCD (binary and ascii)
with its .desc as saveLandmarks writes them, an id-less pair of the earlier format, a PointXYZ file as PCL's
savePCDFileBinary writes it, and the known bad ones.
Each input is the PCD's length (2 bytes, little-endian), the PCD, then the .desc."""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, 'corpus', 'landmark_files')
ID = '0123456789abcdef'


def pcd(n, binary=True, save_id=ID, points=None):
    head = '# .PCD v0.7 - Point Cloud Data file format\n'
    if save_id:
        head += '# kinect_vo_save_id %s\n' % save_id
    head += ('VERSION 0.7\nFIELDS x y z observations\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n'
             'WIDTH %d\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS %s\nDATA %s\n'
             % (n, n if points is None else points, 'binary' if binary else 'ascii'))
    body = b''
    for i in range(n):
        if binary:
            body += struct.pack('<3fI', 0.1 * i, -0.2 * i, 1.0 + i, i + 1)
        else:
            body += ('%g %g %g %d\n' % (0.1 * i, -0.2 * i, 1.0 + i, i + 1)).encode()
    return head.encode() + body


def desc(n, cols=32, save_id=ID, version=2):
    head = 'KINECT_VO_DESCRIPTORS %d %d %d' % (version, n, cols) + (' ' + save_id if version >= 2 else '') + '\n'
    return head.encode() + bytes((i * 7) & 0xff for i in range(n * cols))


def write(name, p, d):
    os.makedirs(OUT, exist_ok=True)
    with open(os.path.join(OUT, name), 'wb') as f:
        f.write(struct.pack('<H', len(p)) + p + d)


if __name__ == '__main__':
    write('binary_3', pcd(3), desc(3))
    write('ascii_3', pcd(3, binary=False), desc(3))
    write('empty', pcd(0), desc(0, cols=0))
    write('legacy_v1', pcd(2, save_id=''), desc(2, version=1))
    write('points_9e18', pcd(2, points='9000000000000000000'), desc(2))
    write('mismatched_ids', pcd(2), desc(2, save_id='fedcba9876543210'))
    write('desc_rows_huge', pcd(1), b'KINECT_VO_DESCRIPTORS 2 18446744073709551615 32 ' + ID.encode() + b'\n')
    pcl_xyz = (b'# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n'
               b'COUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary\n' +
               struct.pack('<6f', 1, 2, 3, 4, 5, 6))
    write('pcl_pointxyz_binary', pcl_xyz, desc(2, version=1))
    write('ascii_out_of_range', pcd(0, binary=False).replace(b'POINTS 0', b'POINTS 1') + b'1e300 nan 1 1e20\n',
          desc(1))
