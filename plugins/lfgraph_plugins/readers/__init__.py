"""Readers of decoded light fields: HCI 4D benchmark folders and generic folders of views."""

from lfgraph import hookimpl
from lfgraph_plugins.readers.stage import Hci4dReader, ViewFolderReader


@hookimpl
def lfgraph_register_readers(register):
    register(Hci4dReader)
    register(ViewFolderReader)
