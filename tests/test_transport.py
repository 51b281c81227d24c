import pytest

from footfall.server import transport


def test_make_keys_then_load_them(tmp_path):
    created = transport.make_keys(tmp_path, ("client", "bob"))
    assert {p.name for p in created} >= {"server.key_secret", "client.key_secret", "bob.key"}
    server = transport.load_server_keys(tmp_path)
    client = transport.load_client_keys(tmp_path)
    bob = transport.load_client_keys(tmp_path, "bob")
    assert client.server_public == server.public
    assert server.authorized == {client.public, bob.public}
    # each key speaks for the name it was made for; the default viewer pair is listed apart
    assert server.operators == {client.public: "client", bob.public: "bob"}
    viewer = transport.load_client_keys(tmp_path, "viewer")
    assert server.viewers == {viewer.public: "viewer"}
    assert transport.make_keys(tmp_path, ("client",)) == []


def test_one_key_under_two_names_and_a_name_in_both_lists_are_refused(tmp_path):
    import shutil

    transport.make_keys(tmp_path, ("ann",))
    shutil.copyfile(tmp_path / "ann.key", tmp_path / "authorized" / "ben.key")
    with pytest.raises(ValueError, match=r"holds the same key as .*ann.key: one key speaks"):
        transport.load_server_keys(tmp_path)
    with pytest.raises(ValueError, match=r"^viewers: 'ann' is already an operator's key"):
        transport.make_keys(tmp_path / "other", ("ann",), ("ann",))


def test_a_keys_folder_without_the_viewer_allow_list_is_named(tmp_path):
    transport.make_keys(tmp_path)
    (tmp_path / "authorized-viewers" / "viewer.key").unlink()
    (tmp_path / "authorized-viewers").rmdir()
    with pytest.raises(ValueError, match=r"authorized-viewers, not found \(footfall keys "):
        transport.load_server_keys(tmp_path)


def test_missing_keys_are_named(tmp_path):
    with pytest.raises(ValueError, match=r"^curve: expected the key file .*server.key_secret"):
        transport.load_server_keys(tmp_path)
    transport.make_keys(tmp_path)
    with pytest.raises(ValueError, match=r"^curve: expected the key .*carol.key_secret"):
        transport.load_client_keys(tmp_path, "carol")
    ephemeral = transport.load_client_keys(tmp_path, "carol", ephemeral=True)
    assert len(ephemeral.public) == 40


def test_scene_address_forms():
    assert transport.parse_scene_address(None) == "tcp://127.0.0.1:5571"
    assert transport.parse_scene_address("host:6000") == "tcp://host:6001"
    assert transport.parse_scene_address("tcp://host:6001") == "tcp://host:6001"
    assert transport.parse_scene_address("ipc:///tmp/x") == "ipc:///tmp/x"


def test_secret_keys_are_private_to_their_owner(tmp_path):
    transport.make_keys(tmp_path, ("client",))
    for name in ("server.key_secret", "client.key_secret"):
        assert (tmp_path / name).stat().st_mode & 0o077 == 0, name
    assert (tmp_path / "server.key").stat().st_mode & 0o044  # public halves stay readable
