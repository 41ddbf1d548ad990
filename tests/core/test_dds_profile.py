"""Core tier: the Fast DDS profile agas sitl and agas replay hand to their processes.

Fast DDS ignores a profile file it cannot parse (it logs an error and keeps its 3 s
defaults), so a broken file shows only as slow discovery. This checks the file parses,
sets exactly the intended values, and that both Fast DDS 2.x and 3.x variables find it.
"""

from __future__ import annotations

from pathlib import Path
import xml.etree.ElementTree as ET

from agas_tools.dds_profile import PROFILE_VARIABLES, with_fastdds_profile
import pytest

NS = {'dds': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def _duration_s(element: ET.Element) -> float:
    sec = element.findtext('dds:sec', namespaces=NS)
    nanosec = element.findtext('dds:nanosec', namespaces=NS)
    assert sec is not None and nanosec is not None
    return int(sec) + int(nanosec) * 1e-9


@pytest.mark.parametrize('prompt', [False, True])
def test_profile_parses_and_sets_only_the_announcement_and_acknowledgement_times(
        tmp_path: Path, prompt: bool) -> None:
    env = with_fastdds_profile({'KEEP': 'me'}, tmp_path, 'replay' if prompt else 'sitl',
                               prompt_acknowledgements=prompt)
    assert env['KEEP'] == 'me'
    paths = {env[name] for name in PROFILE_VARIABLES}
    assert paths == {str(tmp_path / 'fastdds_profile.xml')}
    root = ET.parse(tmp_path / 'fastdds_profile.xml').getroot()
    profiles = root.find('dds:profiles', NS)
    assert profiles is not None
    participants = profiles.findall('dds:participant', NS)
    assert len(participants) == 1 and participants[0].get('is_default_profile') == 'true'
    lease = participants[0].find('dds:rtps/dds:builtin/dds:discovery_config/'
                                 'dds:leaseAnnouncement', NS)
    assert lease is not None and _duration_s(lease) == pytest.approx(0.1)
    writers = profiles.findall('dds:data_writer', NS)
    readers = profiles.findall('dds:data_reader', NS)
    if not prompt:
        assert writers == [] and readers == []
        return
    heartbeat = writers[0].find('dds:times/dds:heartbeatPeriod', NS)
    response = readers[0].find('dds:times/dds:heartbeatResponseDelay', NS)
    assert heartbeat is not None and response is not None
    assert _duration_s(heartbeat) == pytest.approx(1e-3) and _duration_s(response) == 0.0
    assert writers[0].get('is_default_profile') == readers[0].get('is_default_profile') == 'true'
