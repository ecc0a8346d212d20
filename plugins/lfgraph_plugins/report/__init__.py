"""Run reports: one offline HTML page per capture gathering tables, plots and depth images."""

from lfgraph import hookimpl
from lfgraph_plugins.report.stage import HtmlReport


@hookimpl
def lfgraph_register_stages(register):
    register(HtmlReport)
