#!/usr/bin/env python3
"""Writes the committed seed corpora of octomap_sink's fuzz targets (corpus/cloud_to_map, corpus/map_file,
corpus/keyframe_graph):
small valid inputs and the known bad ones, so a short run starts from every branch of the readers.
Run from anywhere; it rewrites the two directories."""
import os
import struct
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
OPTICAL = (-0.5, 0.5, -0.5, 0.5)  # qx qy qz qw: optical frame (z forward) in a z-up world


def cloud_input(points, flags=0, offsets=(0, 4, 8), point_step=16, width=None, height=1, row_step=None,
                pose=(0.0, 0.0, 0.5) + OPTICAL, datatype=7, count=1, pad_to=None):
    width = len(points) if width is None else width
    row_step = width * point_step if row_step is None else row_step
    head = struct.pack('<B', flags)
    for off in offsets:
        head += struct.pack('<IBB', off & 0xffffffff, datatype, count)
    head += struct.pack('<IIII', width & 0xffffffff, height & 0xffffffff, point_step & 0xffffffff,
                        row_step & 0xffffffff)
    head += struct.pack('<7d', *pose)
    data = b''
    for p in points:
        data += struct.pack('<3f', *p) + b'\0' * max(0, point_step - 12)
    if pad_to is not None:
        data = data.ljust(pad_to, b'\0')
    return head + data


def wall(n=8, depth=2.0):
    return [((i - n / 2) * 0.05, (j - n / 2) * 0.05, depth) for j in range(n) for i in range(n)]


def write(directory, name, data):
    os.makedirs(directory, exist_ok=True)
    with open(os.path.join(directory, name), 'wb') as f:
        f.write(data)


def clouds():
    d = os.path.join(HERE, 'corpus', 'cloud_to_map')
    write(d, 'wall', cloud_input(wall()))
    write(d, 'wall_packed_stride12', cloud_input(wall(6), point_step=12))
    write(d, 'wall_no_range_limit', cloud_input(wall(6, depth=40.0), flags=6))
    write(d, 'organised_2_rows', cloud_input(wall(4), width=8, height=2))
    write(d, 'x_offset_4', cloud_input([(0, 0, 0)] * 0, offsets=(4, 8, 12), point_step=16, width=3,
                                      pad_to=48))
    write(d, 'wrapping_offsets', cloud_input(wall(4), offsets=(0xfffffffc, 0, 4)))
    write(d, 'huge_width', cloud_input(wall(2), width=0x40000000, row_step=0))
    write(d, 'far_points', cloud_input([(1e30, 0, 1e30), (0, 0, 1e19), (3e38, -3e38, 1.0)] + wall(2)))
    nan = float('nan')
    write(d, 'nan_points', cloud_input([(nan, 0, 1), (0, nan, 1), (0, 0, nan), (0, 0, 0)] + wall(2)))
    write(d, 'far_pose', cloud_input(wall(2), pose=(1e30, 0, 0) + OPTICAL))
    write(d, 'edge_pose', cloud_input(wall(2), pose=(3276.0, -3276.0, 3276.0) + OPTICAL))
    write(d, 'scaled_quaternion', cloud_input(wall(2), pose=(0, 0, 0, -1.5, 1.5, -1.5, 1.5)))
    write(d, 'big_endian', cloud_input(wall(2), flags=1))
    write(d, 'empty', cloud_input([]))


def graph_input(ids, stamps, poses, revision=8, correction=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)):
    data = struct.pack('<QBBB', revision, len(ids), len(stamps), len(poses))
    data += b''.join(struct.pack('<q', i) for i in ids)
    data += b''.join(struct.pack('<d', t) for t in stamps)
    data += b''.join(struct.pack('<7d', *p) for p in poses)
    return data + struct.pack('<7d', *correction)


def graphs():
    d = os.path.join(HERE, 'corpus', 'keyframe_graph')
    camera = (0.0, 0.0, 0.5) + OPTICAL
    nan = float('nan')
    write(d, 'three_keyframes', graph_input([0, 1, 3], [0.0, 1.0, 3.0], [camera] * 3))
    write(d, 'same_revision', graph_input([0], [0.0], [camera], revision=7))
    write(d, 'lengths_disagree', graph_input([0, 1], [0.0], [camera] * 2))
    write(d, 'ids_descending', graph_input([3, 1], [3.0, 1.0], [camera] * 2))
    write(d, 'nan_pose', graph_input([0, 1], [0.0, 1.0], [camera, (nan,) + camera[1:]]))
    write(d, 'nan_stamp', graph_input([0, 1], [0.0, nan], [camera] * 2))
    write(d, 'far_pose', graph_input([0, 2], [0.0, 2.0], [camera, (1e30, 0.0, 0.0) + OPTICAL]))
    write(d, 'scaled_quaternion', graph_input([2], [2.0], [(0, 0, 0, -1.5, 1.5, -1.5, 1.5)]))
    write(d, 'waiting_keyframe', graph_input([0, 9], [0.0, 9.5], [camera] * 2))
    write(d, 'empty', graph_input([], [], []))


# A few OctoMap trees written by OctoMap itself (a small C++ program, built here with the system compiler).
TREE_WRITER = r"""
#include <octomap/OcTree.h>
#include <fstream>
#include <sstream>
int main(int, char** argv) {
  octomap::OcTree tree(0.1);
  for (int i = 0; i < 6; ++i) tree.updateNode(octomap::point3d(0.1f * i, 0.05f, 1.0f), i % 3 != 0);
  tree.insertRay(octomap::point3d(0, 0, 0), octomap::point3d(0.6f, 0.2f, 0.4f));
  std::string dir = argv[1];
  tree.writeBinary(dir + "/tree.bt");
  tree.write(dir + "/tree.ot");
  std::ofstream(dir + "/tree.binary") << [&] { std::ostringstream o; tree.writeBinaryData(o); return o.str(); }();
  std::ofstream(dir + "/tree.full") << [&] { std::ostringstream o; tree.writeData(o); return o.str(); }();
  octomap::OcTree empty(0.05);
  empty.writeBinary(dir + "/empty.bt");
  empty.write(dir + "/empty.ot");
}
"""


def tree_files():
    d = os.path.join(HERE, 'corpus', 'map_file')
    with tempfile.TemporaryDirectory() as tmp:
        source = os.path.join(tmp, 'writer.cpp')
        with open(source, 'w') as f:
            f.write(TREE_WRITER)
        subprocess.check_call(['g++', '-std=c++17', source, '-o', os.path.join(tmp, 'writer'), '-loctomap',
                               '-loctomath'])
        subprocess.check_call([os.path.join(tmp, 'writer'), tmp])

        def read(name):
            with open(os.path.join(tmp, name), 'rb') as f:
                return f.read()
        # Mode byte (0 .bt file, 1 .ot file, 2 binary payload, 3 full payload), resolution (double), content.
        samples = [('tree_bt', 0, 0.1, read('tree.bt')), ('tree_ot', 1, 0.1, read('tree.ot')),
                   ('empty_bt', 0, 0.1, read('empty.bt')), ('empty_ot', 1, 0.1, read('empty.ot')),
                   ('tree_binary', 2, 0.1, read('tree.binary')), ('tree_full', 3, 0.1, read('tree.full')),
                   ('tree_bt_cut', 0, 0.1, read('tree.bt')[:-5]), ('tree_ot_cut', 1, 0.1, read('tree.ot')[:-3]),
                   ('zero_res_binary', 2, 0.0, read('tree.binary'))]
        bt = read('tree.bt')
        samples.append(('res_on_data_line', 0, 0.1, bt.replace(b'res 0.1\ndata\n', b'res 0.1 data\n')))
        samples.append(('res_nan', 0, 0.1, bt.replace(b'res 0.1', b'res nan')))
        samples.append(('color_tree_id', 1, 0.1, read('tree.ot').replace(b'id OcTree', b'id ColorOcTree')))
        samples.append(('deep_binary', 2, 0.1, b'\xff' * 64))
    for name, mode, res, content in samples:
        write(d, name, struct.pack('<Bd', mode, res) + content)


if __name__ == '__main__':
    clouds()
    graphs()
    tree_files()
