"""Read a drag's ParaView series with ParaView's own reader (PVDReader) and print what it sees:
the times, and per part the points, cells and arrays of one frame.

    pvbatch3.11 --force-offscreen-rendering benchmarks/paraview_read.py DRAG/vtk/drag.pvd

(Debian 12: apt-get install paraview python3-paraview; not needed by the tests, which read the
files with python3-vtk9.)"""
import sys

from paraview.simple import PVDReader, UpdatePipeline, servermanager

reader = PVDReader(FileName=sys.argv[1])
times = list(reader.TimestepValues)
print(f"{len(times)} times from {times[0]:g} s to {times[-1]:g} s")
UpdatePipeline(time=times[-1], proxy=reader)


def show(data, part=[0]):
    if data.IsA("vtkMultiBlockDataSet"):
        for i in range(data.GetNumberOfBlocks()):
            show(data.GetBlock(i))
        return
    point = [
        data.GetPointData().GetArrayName(k) for k in range(data.GetPointData().GetNumberOfArrays())
    ]
    cell = [
        data.GetCellData().GetArrayName(k) for k in range(data.GetCellData().GetNumberOfArrays())
    ]
    print(
        f"part {part[0]} at t = {times[-1]:g} s: {data.GetNumberOfPoints()} points, "
        f"{data.GetNumberOfCells()} cells; point data {', '.join(point) or '-'}; cell data {', '.join(cell) or '-'}"
    )
    part[0] += 1


show(servermanager.Fetch(reader))
