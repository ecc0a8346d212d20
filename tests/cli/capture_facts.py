"""The synthetic capture the command-line tests decode: its size, camera facts, and a sidecar retagger."""

import io
import json
import tarfile

SIZE = (60, 80)  # lenslet rows × cols: a 748 × 1146 sensor crop of the synthetic Illum
N_VIEWS = 15  # the Illum decode: 15 × 15 views
SERIAL, ZOOM, FOCUS = "SYNTH-ILLUM-0001", -1040, -300  # the synthetic camera's defaults
OTHER_ALPHAS = (-1.6, 1.4)


def retag(txt: bytes, *, serial=None, zoom=None, focus=None) -> bytes:
    doc = json.loads(txt)
    frame = doc["master"]["picture"]["frameArray"][0]["frame"]
    if serial is not None:
        frame["privateMetadata"]["camera"]["serialNumber"] = serial
    lens = frame["metadata"]["devices"]["lens"]
    lens["zoomStep"] = lens["zoomStep"] if zoom is None else zoom
    lens["focusStep"] = lens["focusStep"] if focus is None else focus
    return json.dumps(doc).encode()


def add_member(tar, name, data: bytes):
    info = tarfile.TarInfo(name)
    info.size = len(data)
    tar.addfile(info, io.BytesIO(data))
