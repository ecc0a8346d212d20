"""Readers of decoded light fields: HCI 4D benchmark folders, generic folders of views, single images."""

from lfgraph import hookimpl
from lfgraph_plugins.readers.stage import Hci4dReader, ImageFileReader, ViewFolderReader


@hookimpl
def lfgraph_register_readers(register):
    register(Hci4dReader)
    register(ViewFolderReader)
    register(ImageFileReader)
